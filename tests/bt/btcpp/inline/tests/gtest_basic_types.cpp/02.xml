    <root BTCPP_format="4">
       <BehaviorTree>
          <Sequence>
            <AlwaysSuccess/>
          </Sequence>
       </BehaviorTree>
    </root>
