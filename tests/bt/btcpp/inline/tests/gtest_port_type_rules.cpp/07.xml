    <root BTCPP_format="4">
      <BehaviorTree>
        <Sequence>
          <SetBlackboard value="42" output_key="value"/>
          <NodeWithIntPorts input="{value}" output="{result}"/>
        </Sequence>
      </BehaviorTree>
    </root>
  
