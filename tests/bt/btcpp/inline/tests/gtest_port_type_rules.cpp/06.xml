    <root BTCPP_format="4">
      <BehaviorTree>
        <Sequence>
          <NodeWithGenericPorts output="{value}"/>
          <NodeWithIntPorts input="{value}" output="{result}"/>
        </Sequence>
      </BehaviorTree>
    </root>
  
